    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <AlwaysSuccess/>
          </IfThenElse>
       </BehaviorTree>
    </root>
