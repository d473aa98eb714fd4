    <root BTCPP_format="4">
      <BehaviorTree ID="MainTree">
        <ActionWithDefaultEmptyVector />
      </BehaviorTree>
    </root>
  
