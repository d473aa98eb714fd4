    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <AlwaysSuccess/>
          </WhileDoElse>
       </BehaviorTree>
    </root>
